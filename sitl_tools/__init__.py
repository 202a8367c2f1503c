"""SITL tooling: the `coax-sitl` launcher, the one-process runner, scenarios and their metrics,
the paper's reproduction, seeded sweeps and the demo.

It may import the ground station (`gcs_tools`: the demo flies with its client); `gcs_tools`
never imports this package.
"""
