"""The model: what is compiled, what varies, and the published numbers it is compared with.

``vocabulary`` declares the Scenario's closed sets of names (setups, ligament sets, sides, fracture laws,
engines); ``scenario`` the ``Scenario`` (the static structure: a change recompiles); ``build`` the MuJoCo
model of each setup; ``anatomy`` segment lengths, masses and the knee-ligament geometry; ``params`` the
``Params`` (the traced, per-variant inputs with their units and ranges); ``paramsets`` the named parameter
sets and their fit records; ``published`` the seeds' tables; ``data`` the package data and its locator.
"""
