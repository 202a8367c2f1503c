"""Onboard software of the coaxial autopilot.

Layers, each importing only those below it: `control` (pure math) → `guidance` → `commander` →
`mavlink` services, simulator link, fixed-rate loop, logging. Nothing here imports `vehicle_sim`:
the link contract both processes share is the `simlink` package.
"""
