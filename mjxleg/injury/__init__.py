"""Injury metrics and criteria.

``metrics`` holds the running and soft (differentiable) peaks a rollout carries, the rupture times,
the SAE J211/1 CFC filter and the seeds' marker formulas; ``criteria`` the EEVC WG17 legform limits,
the Flex-PLI (UN R127) and Euro NCAP scoring, and AIS from ligament strain.
"""
