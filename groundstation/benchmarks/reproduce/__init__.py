"""``groundstation reproduce``: the paper's figures, ours beside its claims.

One module per experiment (``drunken``: Figs 3 and 4; ``holding``: Fig. 5a-d;
``catmouse``: Fig. 7), each a function of a ``Size`` that returns plain data
(parameters, numbers, claims with holds / does not hold); ``figures`` draws them
(matplotlib, imported only there); ``runner`` runs them, writes JSON and PNG and
prints the summary. The iLQG baseline flies through ``ilqg_planner``, an adapter
that lets the existing closed loops (``point_mass``, ``virtual_flight``) fly it in
place of the PI planner. docs/reproduction.md reports a full run.
"""
