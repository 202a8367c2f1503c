# Stress case: the profiles read literally in N and N·m ("physical"). The moments are 6–8× beyond
# what the swashplate can produce (docs/model.md#disturbances): expected to be infeasible.
name: paper_physical
inertia_scale: 1.5
initial:
  pos: [0.0, 0.0, 0.5]
  euler: [0.0, 0.0, 0.3]
disturbances:
  - {type: paper_force, reading: physical}
  - {type: paper_moment, reading: physical}
