# Spare 10 of config/paper_with_spare.yaml joins at t = 15 s (formation simulate --reconfigure).
joins:
  - { join: [10], switch_at_tick: 1500 }
