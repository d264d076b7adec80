# An overlay on config/thesis.yaml: the calibration at full size as a sequential design
# (docs/calibration.md), within 12 core-hours on a 2-core machine and resumable:
#   snakemake -j2 calibrate --configfile config/thesis.yaml config/calibrate_sequential.yaml
#   snakemake -n calibrate --configfile config/thesis.yaml config/calibrate_sequential.yaml   # plan, cost
# What the experiment measured is fixed at its measured values: the disks (elastic line
# contacts, E = 4.8 MPa, the scene's restitution target e = 0.7 at 0.5 m/s, SPEC section 2) with
# friction 0.75, the middle of the measured 0.7-0.8 (thesis-values: friction_measured). What it
# did not measure is fitted: the plate coupling. The plates of an upright cell carry no weight,
# only the wedge's load (plates.load: 0), so the face friction is mu_p * kappa * sum |F_n| and
# mu_p and kappa act only as their product; mu_p is held at 0.5 and kappa (plates.wedge) fitted
# on a log scale, mu_p kappa = 0.5 * wedge. The README's hand runs (mu = 0.4 and 0.74) bracket it:
# at 4.5 cm mu_p kappa = 0.0125 left the fluxes 2-7 % low at mu = 0.4 and 0.025 left them a fifth
# low; at 2.9 cm 0.0125 jammed the 15 and 60 deg runs for good (seed 0) where half of it kept the
# taps freeing the jams (runs that jam for good enter the fit as censored). mu from 0.4 to 0.74
# slows both angles by 6-7 % with the same angle ratio (1.35 / 1.36), so mu and mu_p kappa are one
# level parameter for these data and only one of them can be fitted: the one the experiment did
# not measure.
# Round 0 runs two values (mu_p kappa = 0.003 and 0.01); round 1 fits them and runs the ends of
# the estimate's 95 % interval, round 2 the estimate itself; a round stops the design early once
# that interval is within a factor 10^0.2 = 1.58 of mu_p kappa (5 % in flux at the measured
# sensitivity, d ln flux / d ln mu_p kappa = -0.15). Five points of five cases: 25 runs, about
# 8 core-hours at the measured throughput (campaign.calibration_cost; snakemake -n prints it). One seed a point: at full size the seeds differ by 0.1-0.4 % in empty
# time, and the 2.9 cm windows are sized to 3 % (the proposals add seeds only where a case
# scatters more than seed_tolerance, 3 %).
preset:
  name: thesis_sequential
  description: >
    The thesis' study (config/thesis.yaml), calibrated at full size in rounds: disks with the
    measured friction between plates that carry only the wedge's load, the plate coupling fitted
    on a log scale to the experiment's lines and quoted empty time at 2.9 and 4.5 cm.
calibration:
  scene: {container: {width: 0.43, height: 1.2}, particles: {count: 8750}, time: {max_time: 400.0}}
  model:
    friction: {particle: 0.75}
    plates: {load: 0.0, friction: 0.5}
  # null removes the thesis preset's box parameters (an overlay cannot delete keys)
  parameters:
    friction.particle: null
    plates.friction: null
    plates.wedge: [0.002, 0.05]
  design:
    method: sequential
    initial: [0.006, 0.02]
    rounds: 3
    per_round: [2, 1]
    tolerance: 0.2
    budget_core_hours: 12.0
  seeds: 1
  openings: [0.029, 0.045]
  checks: [{angle: 0, opening: 0.029}]
  observable: flowing_time
  flux_ratio: 1.0
  reference_flux_ratio: 1.0
  reference: false
  discrepancy: 0.03
  window: {below: 0.035, start: 0.05, length: 0.2, rel_error: 0.03, wake: 0.5}
