# The paper's case c, plant side: cases a/b plus white Gaussian sensor noise (docs/model.md#sensors):
# σ = 0.1 on position and velocity, σ = 0.01 on attitude and body rates, a new sample every step.
name: paper_c
inertia_scale: 1.5
seed: 1
initial:
  pos: [0.0, 0.0, 0.5]
  euler: [0.0, 0.0, 0.3]
sensors:
  state:
    noise: paper_c
disturbances:
  - {type: paper_force, reading: normalized, onsets: [10.0, 30.0, 40.0]}
  - {type: paper_moment, reading: normalized, onsets: [10.0, 10.0, 10.0]}
