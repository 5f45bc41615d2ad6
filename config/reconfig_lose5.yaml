# A reconfiguration schedule for `formation simulate config/paper_example.yaml --reconfigure FILE`
# (issue 19): follower 5 is lost for good at t = 15 s (tick 1500 at 100 Hz). The survivors'
# design (`formation redesign config/paper_example.yaml --lose 5`) applies 0.1 s later. In between
# (degraded ticks) 5 and every follower whose sweep passes through it (3, 4, 6, 7, 8, 9) stand still.
losses:
  - { lose: [5], lost_at_tick: 1500, switch_at_tick: 1510 }
