"""An evaluation episode's env reset that a second run repeats exactly."""


def seeded_reset(env, seed=None, options=None):
    """env.reset(seed=, options=) with the env's action space seeded from the same seed first. A maze env's reset
    settles the agent at the goal with a few random actions from its action space before it records the goal
    observation, so that, unseeded, an AntMaze goal's joint angles and velocities (all but its xy) differ from run
    to run. A manipulation env builds a new, unseeded action space at every access: its goal's arm dims still vary
    (evaluation/protocol.protocol_resets)."""
    if seed is not None:
        env.action_space.seed(int(seed))
    return env.reset(seed=seed, options=options)
