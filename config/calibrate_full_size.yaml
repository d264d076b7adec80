# Superseded by config/calibrate_sequential.yaml (docs/calibration.md): 12 core-hours, not ~125.
# An overlay on config/thesis.yaml: its calibration at full size (docs/analyses.md#calibration),
#   snakemake -j2 calibrate --configfile config/thesis.yaml config/calibrate_full_size.yaml
# The 25 cm box does not keep the full hopper's rate, so every designed run is the thesis' own
# container and fill, with no box correction. A run's flux is its fill over its empty time less
# the stops between each jam and the tap that freed it: at 2.9 cm these plates jam, and the
# stops, whose length is the release rule's, took half the simulated time;
# at 4.5 cm nothing jammed and it is the experiment's fill over empty time.
# The plates carry no weight (an upright cell: the disks' weight is in their plane), only the
# wedge's load, so plate friction and wedge act as their product mu_p * kappa: kappa = 0.1 with
# the preset's plates.friction range [0, 1] spans mu_p * kappa over 0-0.1.
# Measured cost (one core a run): 16-31 min a 4.5 cm run; a 2.9 cm run covers
# about 3 s of simulated time in 5 minutes and, with its stops, needs 60-100 s of it: 2-4 hours.
# Of the order of 150 core-hours in all, far beyond 2 cores: on the SLURM profile each of the
# 104 runs is its own job (one whose time limit ends it saves its checkpoint and resumes).
preset:
  name: thesis_full_size
  description: >
    The thesis' study (config/thesis.yaml), calibrated at full size: disks between plates that
    carry only the wedge's load, fitted to the experiment's Beverloo lines at 2.9 and 4.5 cm.
calibration:
  scene: {container: {width: 0.43, height: 1.2}, particles: {count: 8750}, time: {max_time: 400.0}}
  model: {plates: {load: 0.0, wedge: 0.1}}
  observable: flowing_time
  flux_ratio: 1.0
  reference_flux_ratio: 1.0
  openings: [0.029, 0.045]
