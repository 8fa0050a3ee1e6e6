"""mjxleg: batched, differentiable pedestrian lower-limb impact simulation on MuJoCo MJX."""
