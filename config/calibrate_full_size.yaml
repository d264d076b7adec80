# An overlay on config/thesis.yaml: its calibration at full size (README "Calibration"),
#   snakemake -j2 calibrate --configfile config/thesis.yaml config/calibrate_full_size.yaml
# The 25 cm box does not keep the full hopper's rate, so every designed run is the thesis' own
# container and fill, and its flux is the experiment's (fill over empty time, jams and all): no
# box correction. The plates carry no weight (an upright cell: the disks' weight is in their
# plane), only the wedge's load, so plate friction and wedge act as their product mu_p * kappa;
# kappa = 0.1 with the preset's plates.friction range [0, 1] spans mu_p * kappa over 0-0.1.
# Measured cost here (2026-12-17): 13-45 min a run on one core, about 40 core-hours for the 104
# runs; on the SLURM profile each run is its own job.
preset:
  name: thesis_full_size
  description: >
    The thesis' study (config/thesis.yaml), calibrated at full size: disks between plates that
    carry only the wedge's load, fitted to the experiment's Beverloo lines at 2.9 and 4.5 cm.
calibration:
  scene: {container: {width: 0.43, height: 1.2}, particles: {count: 8750}, time: {max_time: 400.0}}
  model: {plates: {load: 0.0, wedge: 0.1}}
  observable: empty_time
  flux_ratio: 1.0
  reference_flux_ratio: 1.0
  openings: [0.029, 0.045]
