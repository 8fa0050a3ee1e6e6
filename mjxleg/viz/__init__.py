"""Pictures: plots of sweep tables, figures from plain arrays, and offscreen renders of the model.

``plots`` holds the matplotlib helpers for sweep tables (peak against a parameter, risk maps, saving);
``figures`` the figures drawn from plain arrays (numpy and matplotlib only); ``worker`` a child process
that imports matplotlib while a study runs and draws one of ``figures``; ``render`` the offscreen
pictures of a variant with ``mujoco.Renderer``.  Everything draws on ``matplotlib.figure.Figure``
objects, so no backend is chosen.
"""
