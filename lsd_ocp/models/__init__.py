"""Symbolic CasADi models: tyre, differential and vehicle.

Every model is a pure function of CasADi symbols (it works on SX, MX and floats alike), with SI
units and the thesis equation numbers in its docstring.  A ``build_*`` factory wraps each model
once as a :class:`casadi.Function` with named inputs and outputs; problem builders ``map`` those
Functions over the corners of the car and over the nodes of a mesh.
"""
