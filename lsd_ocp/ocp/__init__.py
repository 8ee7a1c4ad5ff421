"""Transient minimum-time optimal control (thesis Chapter 7) by direct collocation.

Modules: :mod:`~lsd_ocp.ocp.collocation` (coefficients), :mod:`~lsd_ocp.ocp.problem` (OCP
model per differential mode and the transcription), :mod:`~lsd_ocp.ocp.guess` (initial
guesses), :mod:`~lsd_ocp.ocp.solve` (IPOPT), :mod:`~lsd_ocp.ocp.result` (result object and
HDF5 group ``lap``), :mod:`~lsd_ocp.ocp.plots` (PNG figures), :mod:`~lsd_ocp.ocp.parameters`
(the named NLP parameters).  :func:`lsd_ocp.ocp.strategy.solve_lap` ties them together (mesh
sequence, locked warm start, homotopy, cold retry); the ``lap`` job
(:func:`lsd_ocp.jobs.lap_transient.run_transient`) calls it and writes the files; see
``docs/ocp.md``.
"""
