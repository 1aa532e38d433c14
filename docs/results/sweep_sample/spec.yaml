# A sample study (README, "Studies beyond one machine"): the paper's Table 3 design on the
# three road classes of its drive, four speeds, four seeds, passive and the three semi-active laws.
# Run: sweep docs/results/sweep_sample/spec.yaml --out docs/results/sweep_sample
model: dva
road: [B, C, D]
speed_kmh: [40.0, 60.0, 80.0, 100.0]
seed: {count: 4}
duration: 10.0
params: ../../../ros2_ws/src/iwm_core/iwm_core/config/paper_table3.yaml
controller: [passive, skyhook, groundhook, hybrid]
