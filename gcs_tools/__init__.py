"""Ground-side tools: the coax-gcs CLI, mission files, the SITL launcher, scenarios and plots."""
