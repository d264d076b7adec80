# A micro campaign for the end-to-end workflow test: every rule, tiny scenes.
preset: {name: micro, quick: true, description: "Micro campaign for tests.", leaves_out: "Almost everything."}
threads_per_run: 1
scene:
  container: {width: 0.10, height: 0.20}
  particles: {count: 120}
  time: {max_time: 10.0}
  jam: {window: 0.15, max_failed_kicks: 3}
  output: {frames_per_second: 10, forces_at_jams: 1, force_times: [0.05]}
grid:
  angles: [60]
  openings: [0.026, 0.032, 0.04]
  models: [plastic]
  seeds: [0]
survival:
  - {angle: 60, opening: 0.026, model: plastic, seeds: [0, 1]}
snapshot: {angle: 60, opening: 0.04, model: plastic, seed: 0}
