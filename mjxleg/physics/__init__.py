"""The force laws and the rigid-body engine of a step.

``forces`` holds the elastic and damping laws (series springs, ligaments, contact, friction);
``curves`` the numpy algebra of force-penetration characteristics; ``loads`` the limb's custom forces
applied at each step; ``knee`` the knee pose, soft tissue and settled initial pose; ``knee_geometry`` the
ligament lengths and strains of a knee pose (closed-form, for the criteria study); ``fracture`` the carried
bone damage of seed 000; ``dynamics`` our rigid-body engine for these tree models, checked against MuJoCo C.
"""
