"""Quasi-steady-state (QSS) methods: GG envelopes (thesis Chapter 5), the feasibility grid and
handling maps inside them (Chapter 6), and the QSS lap time (Sec 5.3)."""
