"""Onboard software of the coaxial autopilot.

Layers, each importing only those below it: `control` (pure math) → `guidance` → `commander` →
`mavlink` services, simulator link, fixed-rate loop, logging. `control` never imports
`vehicle_sim`.
"""
