"""Transient minimum-time optimal control (thesis Chapter 7) by direct collocation.

Modules: :mod:`~lsd_ocp.ocp.collocation` (coefficients), :mod:`~lsd_ocp.ocp.problem` (OCP
model per differential mode and the transcription), :mod:`~lsd_ocp.ocp.guess` (initial
guesses), :mod:`~lsd_ocp.ocp.solve` (IPOPT), :mod:`~lsd_ocp.ocp.result` (result object and
HDF5 group ``lap``), :mod:`~lsd_ocp.ocp.plots` (PNG figures).  The job that ties them together
is :func:`lsd_ocp.jobs.lap_transient.run_transient`; see ``docs/ocp.md``.
"""
