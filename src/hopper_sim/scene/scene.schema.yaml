# The scene config (SI units). Defaults are the thesis scene (docs/model.md#scene).
# Checked by hopper_sim.scene.config.resolve before anything runs (hopper-sim validate, run and the
# workflow): every number must be finite (.nan, .inf refused, also in lists); an integer key takes
# an integral float too (300.0, 1e3), stored as an int; further rules are in the descriptions.
$schema: "https://json-schema.org/draft/2020-12/schema"
type: object
additionalProperties: false
properties:
  container:
    type: object
    additionalProperties: false
    properties:
      width: {type: number, exclusiveMinimum: 0, default: 0.43, description: "m, between the side walls"}
      height: {type: number, exclusiveMinimum: 0, default: 1.2,
               description: "m, outlet to top; thesis: about 1 m, but its 8750-particle fill needs ~1.03 m at 60 deg"}
    default: {}
  hopper:
    type: object
    additionalProperties: false
    properties:
      angle: {type: number, minimum: 0, maximum: 80, default: 60.0,
              description: "degrees between each inclined wall and the horizontal; 0 = flat bottom. Above 0, at least asin(d / (container.width - 3 fill.gap)), d the largest diameter with its spread: the fill's rows keep d / (2 sin(angle)) from each inclined wall (about 4.5 deg in a 10 cm container)"}
      opening: {type: number, exclusiveMinimum: 0, default: 0.045,
                description: "m, outlet width D, below container.width; below the smallest (largest) particle diameter it is warned about: nothing (the large mode) can leave"}
    default: {}
  particles:
    type: object
    additionalProperties: false
    properties:
      count: {type: integer, minimum: 1, default: 8750,
              description: "number of particles; the settled fill (packing 0.82) must fit in the container"}
      diameters: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 1,
                  default: [0.0077, 0.00602], description: "m, one per mode"}
      fractions: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 1,
                  default: [0.38, 0.62],
                  description: "number fractions, one per diameter; must sum to 1 within 1e-6 (refused otherwise, never renormalised silently)"}
      spread: {type: number, minimum: 0, maximum: 0.3, default: 0.0,
               description: "relative standard deviation of the diameter inside each mode (uniform)"}
      density: {type: [number, "null"], exclusiveMinimum: 0, default: 1035.0, description: "kg m-3"}
      total_mass: {type: [number, "null"], exclusiveMinimum: 0, default: null,
                   description: "kg; if set, the density is chosen to give it (density must be null)"}
      shape: {enum: [sphere, disk], default: sphere,
              description: "sphere: Hertz point contacts, a sphere's mass and inertia (thesis); disk: cylinders of the given thickness standing between the plates, Hertz line contacts (Johnson eq. 5.36), a disk's mass and inertia"}
      thickness: {type: number, exclusiveMinimum: 0, default: 0.0032, description: "m, disks only: the cylinders' length (the experiment's PSM sheet: 0.32 cm)"}
    default: {}
  material:
    type: object
    additionalProperties: false
    properties:
      model: {enum: [elastic, plastic, restitution], default: plastic,
              description: "normal law: elastic = Hertz + beta alpha alpha_dot (thesis eq. 2.5); plastic = Thornton & Ning (spheres only); restitution = Hertz + gamma sqrt(m* dF/dalpha) alpha_dot, the same restitution at every speed (LIGGGHTS coefficientRestitution)"}
      youngs: {type: number, exclusiveMinimum: 0, default: 4.8e6, description: Pa}
      poisson: {type: number, exclusiveMinimum: -1, maximum: 0.5, default: 0.5}
      damping: {type: [number, "null"], minimum: 0, default: null,
                description: "beta of the elastic law (kg m-1 s-1); null: from the restitution target"}
      yield_force: {type: [number, "null"], exclusiveMinimum: 0, default: null,
                    description: "F_y of the plastic law (N); null: from the restitution target"}
      damping_ratio: {type: [number, "null"], minimum: 0, default: null,
                      description: "gamma of the restitution law (dimensionless); null: from the restitution target"}
      restitution:
        type: object
        additionalProperties: false
        properties:
          target: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.7}
          at_speed: {type: number, exclusiveMinimum: 0, default: 0.5, description: "m s-1"}
        default: {}
      tangential: {enum: [mindlin, constant], default: mindlin}
      tangential_reference_overlap: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.01,
                                     description: "alpha_ref / R* for the constant k_t0"}
    default: {}
  walls:
    type: object
    additionalProperties: false
    properties:
      youngs: {type: [number, "null"], exclusiveMinimum: 0, default: null, description: "Pa; null: rigid"}
      poisson: {type: number, exclusiveMinimum: -1, maximum: 0.5, default: 0.0}
    default: {}
  friction:
    type: object
    additionalProperties: false
    properties:
      particle: {type: number, minimum: 0, default: 0.5}
      wall: {type: number, minimum: 0, default: 0.5}
    default: {}
  rolling:
    type: object
    additionalProperties: false
    properties:
      model: {enum: [none, epsd2], default: none,
              description: "rolling resistance: none (thesis), or an elastic-plastic rolling spring k_r = 2.25 mu_r^2 R*^2 k_n capped at mu_r R* F_n (LIGGGHTS epsd2)"}
      friction: {type: number, minimum: 0, default: 0.0,
                 description: "mu_r, dimensionless: a particle on an incline rolls only above atan(mu_r)"}
    default: {}
  plates:
    type: object
    additionalProperties: false
    properties:
      friction: {type: number, minimum: 0, default: 0.0,
                 description: "mu_p of the particles on the front and back plates; 0: no face friction (thesis)"}
      load: {type: number, minimum: 0, maximum: 1, default: 0.0,
             description: "plate load N as a fraction of each particle's weight (both plates together); the face friction is static: an elastic spring per particle (Mindlin's stiffness of the faces' Hertz contacts under N), capped at mu_p N, so that the plates hold a particle at rest below the Coulomb limit and it slides at mu_p N above it (docs/model/plate-friction.md)"}
      wedge: {type: number, minimum: 0, maximum: 1, default: 0.0,
              description: "further plate load per unit of the normal contact forces on the particle (particles and walls; both plates together): disks wedged between the plates press on them in proportion to the in-plane forces that squeeze them. N = load * m g + wedge * sum |F_n|; 0: none"}
    default: {}
  time:
    type: object
    additionalProperties: false
    properties:
      dt: {type: [number, "null"], exclusiveMinimum: 0, default: null,
           description: "s; null: automatic. A given dt above the engine's stability limit, 0.5 * min(Hertz contact time, Rayleigh time), is refused, one above twice the automatic step warned about"}
      safety: {type: [number, "null"], exclusiveMinimum: 0, maximum: 0.4, default: null,
               description: "dt = safety * min(contact time, Rayleigh time); null: the normal law's default for the shape, the cheapest whose restitution stays within 1 % of a finely resolved collision (0.2 for the thesis' elastic and plastic spheres; 0.125 for elastic disks, the calibration's, where the discharge rate, jams and stop time between plates are the same at half the step and 0.15 takes the restitution to 1.4 %; 0.1 for restitution spheres, 0.04 for restitution disks). At most 0.4: the largest fraction the work-precision study (snakemake verify, safeties 0.025-0.4) runs, and there stable on the binary collision (errors up to 3 %, against 0.65 % at the default) and on the small hopper's discharge; larger ones are untested and near the 0.5 stability limit of a user dt (1.0 blows up)"}
      impact_speed: {type: number, exclusiveMinimum: 0, default: 1.0,
                     description: "m s-1, largest expected impact speed for the Hertz time"}
      integrator: {enum: [verlet, verlet_predicted, euler], default: verlet,
                   description: "velocity Verlet; the same with velocity-dependent forces from a predicted full-step velocity; or explicit Euler (first order, for the work-precision study)"}
      max_time: {type: number, exclusiveMinimum: 0, default: 300.0,
                 description: "s of discharge; a run not empty by then is censored"}
      stop_after_fraction: {type: number, exclusiveMinimum: 0, maximum: 1,
                            description: "fraction of the fill's particles out after which the run stops as at max_time (status max_time: censored, not emptied), for an observable that needs only the first part of a discharge (the calibration's window flux at small openings); unset: none. No default, so that scenes without it keep their identity"}
      check_interval: {type: number, exclusiveMinimum: 0, default: 0.002,
                       description: "s between exit/jam checks"}
    default: {}
  fill:
    type: object
    additionalProperties: false
    properties:
      gap: {type: number, minimum: 0, default: 0.0005, description: "m, clearance when placing"}
      drag: {type: number, minimum: 0, default: 20.0, description: "s-1, background drag while settling"}
      kinetic_energy: {type: number, exclusiveMinimum: 0, default: 1.0e-9,
                       description: "J per particle: settled when the mean kinetic energy is below"}
      max_time: {type: number, exclusiveMinimum: 0, default: 5.0, description: "s"}
    default: {}
  jam:
    type: object
    additionalProperties: false
    properties:
      window: {type: number, exclusiveMinimum: 0, default: 0.3, description: "s without an exit"}
      speed: {type: number, exclusiveMinimum: 0, default: 0.01,
              description: "m s-1: rms speed near the outlet below which the flow has stopped"}
      release: {enum: [kick, tap, none], default: tap,
                description: "how a jam is released: kick (random velocities), tap (the same velocity pulse to every particle, a blow on the hopper), none (the run ends at its first jam)"}
      kick_speed: {type: number, exclusiveMinimum: 0, default: 0.05, description: "m s-1, first kick of a jam"}
      kick_growth: {type: number, minimum: 1, default: 1.5,
                    description: "factor on the kick speed after each kick that released nothing"}
      kick_speed_max: {type: number, exclusiveMinimum: 0, default: 0.3, description: "m s-1"}
      kick: {enum: [all, outlet], default: all, description: "which particles are kicked"}
      tap_speed: {type: number, exclusiveMinimum: 0, default: 0.05, description: "m s-1, first tap of a jam"}
      tap_growth: {type: number, minimum: 1, default: 1.5,
                   description: "factor on the tap speed after each tap that released nothing"}
      tap_speed_max: {type: number, exclusiveMinimum: 0, default: 0.3, description: "m s-1"}
      tap_angle: {type: number, minimum: -180, maximum: 180, default: 90.0,
                  description: "degrees from the upward vertical towards +x of the pulse the grains get relative to the walls (180: down, as a blow from below on the hopper gives)"}
      max_energy: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.5,
                   description: "cap on the kinetic energy a kick or tap adds, in units of M g d (the energy that lifts the remaining bed by one mean diameter)"}
      radius: {type: number, exclusiveMinimum: 0, default: 0.1,
               description: "m from the outlet centre: the region whose rms speed says the flow stopped, and that kick = outlet kicks"}
      max_failed_kicks: {type: integer, minimum: 1, default: 20,
                         description: "consecutive kicks or taps that release nothing before the run ends as a permanent jam"}
    default: {}
  empty:
    type: object
    additionalProperties: false
    properties:
      exit_margin: {type: number, exclusiveMinimum: 0, default: 0.02,
                    description: "m below the outlet at which a particle leaves the simulation"}
      flat_residual_fraction: {type: number, minimum: 0, maximum: 1, default: 0.2,
                               description: "theta = 0: emptied if the residual is at most this fraction"}
      flat_window: {type: number, exclusiveMinimum: 0, default: 2.0,
                    description: "theta = 0: s of quiet (at most flat_trickle exits) that end the flow"}
      flat_trickle: {type: integer, minimum: 0, default: 2,
                     description: "theta = 0: exits allowed in a quiet stretch (spheres roll out one by one)"}
      release_wake: {type: number, minimum: 0, default: 0.5,
                     description: "theta = 0: s after a kick or tap in which exits are its doing, not flow, for the quiet-stretch rule"}
    default: {}
  output:
    type: object
    additionalProperties: false
    properties:
      frames_per_second: {type: number, minimum: 0, default: 30, description: "0: no frames"}
      forces_at_jams: {type: [integer, "null"], minimum: 0, default: null,
                       description: "force snapshots at the first N jams; null: at every jam"}
      force_times: {type: array, items: {type: number, minimum: 0}, default: [1.0, 3.0],
                    description: "s: force snapshots while flowing"}
      checkpoint_interval: {type: [number, "null"], exclusiveMinimum: 0, default: 300.0,
                            description: "s of wall time between checkpoints of the discharge (resume with --resume); null: none"}
    default: {}
  neighbor:
    type: object
    additionalProperties: false
    properties:
      skin: {type: number, exclusiveMinimum: 0, maximum: 2, default: 0.15,
             description: "neighbour-list skin of a particle at rest, fraction of the smallest diameter; only a matter of speed, never of the result. 0.15 with a horizon of 40 steps was the fastest on the thesis case (benchmarks/whole_run.py, docs/performance.md); with no horizon 0.5 was"}
      horizon: {type: integer, minimum: 0, default: 40,
                description: "steps: each particle's half skin grows by the distance it covers in this many steps at its speed when the list is built (at most the smallest diameter), so fast particles stop forcing rebuilds and slow ones keep short rows; 0: one skin for all. Only a matter of speed, never of the result"}
      sort_every: {type: integer, minimum: 0, default: 1000,
                   description: "steps between renumberings of the particles by place (neighbor.sort_order through cells a largest diameter wide, as LAMMPS' atom_modify sort), so that each thread's share of the particles stays one patch of the hopper as the flow mixes them; every contact keeps its history, the output names particles by their own index. 0: never. It changes the order of the force sums, so the result's last bits (docs/performance.md#renumbering-by-place)"}
      sort_order: {enum: [rows, hilbert], default: rows,
                   description: "the walk through the cells that renumbering follows: rows from the bottom, each the other way from the last (horizontal bands: on the flowing thesis hopper the fewest list entries between the threads' chunks), or a Hilbert curve (compact patches)"}
    default: {}
  overlap:
    type: object
    additionalProperties: false
    properties:
      record: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.1,
               description: "overlap / smaller radius above which a contact is counted as deep (recorded, not an error)"}
      check: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.3,
              description: "overlap / smaller radius above which a contact still closing on the time scale of a contact is a numerical runaway"}
      limit: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.9,
              description: "overlap / smaller radius at which any contact stops the run: the particles would pass through each other or the wall"}
    default: {}
  seed: {type: integer, minimum: 0, maximum: 18446744073709551615, default: 0,
         description: "seed of the fill's random draws; at most 2^64 - 1, the largest integer a netCDF attribute holds (the run file's seed, an unsigned 64-bit integer above 2^63 - 1)"}
  threads: {type: integer, minimum: 1, default: 1,
            description: "numba threads; validate and run also refuse more than numba allows on the machine (numba.config.NUMBA_NUM_THREADS)"}
  chunks: {type: integer, minimum: 1, maximum: 256, default: 4,
           description: "fixed work split of the force loop: results depend on it, never on the thread count; more threads than chunks stay idle (each chunk costs one force buffer: 4 cost ~5 % on one thread against 1)"}
