"""The paper's math as small pure functions: prior, G/g, time grids, Heun steps, losses, OT pairing."""
