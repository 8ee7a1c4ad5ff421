"""Quasi-steady-state (QSS) methods: GG envelopes (thesis Chapter 5), the feasibility grid and
handling maps inside them (Chapter 6), and the QSS lap time (Sec 5.3); :mod:`.pipeline` is the
one GG-V map -> QSS lap path that the jobs, the sweeps and the transient guess call."""
