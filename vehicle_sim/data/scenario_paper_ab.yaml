# The paper's cases a and b, plant side (docs/model.md#disturbances): the observer on/off is the
# autopilot's choice.
# ξ(0) = (0, 0, 0.5) m, ψ(0) = 0.3 rad, ΔJ = 0.5 J (plant J_true = 1.5 J), normalized reading of
# the force and moment profiles, literal Sine × Step onsets (x 10 s, y 30 s, z 40 s; moments 10 s).
name: paper_ab
inertia_scale: 1.5
initial:
  pos: [0.0, 0.0, 0.5]
  euler: [0.0, 0.0, 0.3]
disturbances:
  - type: paper_force
    reading: normalized
    onsets: [10.0, 30.0, 40.0]
    amplitude: [1.0, 1.0, 1.0]
    omega: 0.1
    start: absolute
  - type: paper_moment
    reading: normalized
    onsets: [10.0, 10.0, 10.0]
    amplitude: [0.3, 0.3, 0.5]
    omega: 0.1
    start: absolute
