"""The planner: one package for everything between a trained run and the env's actions.

planner.py      Planner, built once per run: the networks, their params, the planner and routing configs
mcplanner.py    Alg. 2: N candidates, scoring by terminal error and the critic, top-m latent refinement
decision.py     the two levels in environment time: coarse plan at a stride that spans the distance, dense plan
routing/        far goals through dataset states: waypoints, their graph, sight, teleporters, step scale,
                and the per-run files they are drawn from
closed_loop.py  batched envs, replanning every planner.replan_every steps
query.py        one timed start-goal query (`mcplanner plan`)
baselines/      other planners on the same backbone, one file each
"""
