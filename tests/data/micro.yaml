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
verify:
  safeties: [0.05, 0.1, 0.2, 0.3, 0.4]
  reference_safety: 0.025
  speeds: [0.5]
  seeds: [0, 1]
  scene: {particles: {count: 120}, container: {width: 0.1, height: 0.2}}
  stability_cases: [impact_1_m_s, impact_10_m_s, user_dt_30x_automatic]
  plates: {seeds: [0, 1], scene: {particles: {count: 60, shape: disk}, time: {max_time: 1.0}}}
