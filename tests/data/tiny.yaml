# A tiny hopper for tests: 150 thesis particles, 10 cm wide.
container: {width: 0.10, height: 0.20}
hopper: {angle: 60.0, opening: 0.04}
particles: {count: 150}
time: {max_time: 10.0}
output: {frames_per_second: 10, force_times: [0.1]}
