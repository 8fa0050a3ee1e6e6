"""The physical test rigs, each a model and the ``rollout.loop.Rig`` that runs it.

``components`` holds the PMHS component rigs (a bone in 3-point bending with a preload, the knee in 4-point
valgus bending), functions of their set-up; ``legform`` is the EEVC WG17 legform (its own model, force laws
and rig); ``kajzer`` the shearing and
bending rigs of seed 002 (``Scenario(setup="kajzer")``: their parameters and the marker readings);
``bunketorp`` the car fronts of seed 000's leg-specimen tests (configurations, bumper characteristics,
their Params and the recorded fit).  A rig builds and runs; fits of a rig's inputs live with the study
that runs them (``studies/``), the published tables in ``model.published``.
"""
