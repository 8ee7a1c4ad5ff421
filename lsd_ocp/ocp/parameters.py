"""Named parameter vectors of the transient OCP: which name lives in which slice.

The NLP's parameter vector ``p`` (``OcpProblem.p0``) and the parameter input ``params`` of the
OCP model Functions (``"ocp_rhs"``, ``"ocp_outputs"``, ``"ocp_load_residual"``) are laid out
by a :class:`~lsd_ocp.models.parameters.ParameterLayout`.  Code reads and writes parameters by
name (``problem.parameter("friction")``, ``problem.set_parameters(friction=0.85)``), never by
position, so new parameters can be appended to a layout without changing its callers.

The model's layout (:data:`MODEL_PARAMETERS`) is the prefix of the NLP's
(:meth:`~lsd_ocp.models.parameters.ParameterLayout.extended`); the NLP appends the mesh data:

======================  ======  ====================================================================
name                    size    meaning
======================  ======  ====================================================================
``friction``            1       road friction scale λμ (Sec 7.3.1), -
``eps_dw``              1       width of the regularised Coulomb clutch law, rad/s
``h``                   1       mesh step, m
``nominal_time``        1       time the objective is divided by, s
``kappa``               N d     track curvature at the collocation points, 1/m
``kappa_start``         1       track curvature at s = 0 (the open start's load residual), 1/m
``h_ratio``             N       interval lengths divided by ``h``, -
``friction_profile``    N d     road friction at the collocation points relative to ``friction``
                                (friction sectors; the point model's λμ is ``friction`` times it), -
``friction_start``      1       the same at s = 0 (the open start's load residual), -
======================  ======  ====================================================================
"""

from __future__ import annotations

from lsd_ocp.models.parameters import ParameterLayout

__all__ = ["MODEL_PARAMETERS"]

#: Parameters of the OCP model Functions (input ``params``), the prefix of the NLP's layout.
MODEL_PARAMETERS = ParameterLayout((("friction", 1), ("eps_dw", 1)))
