# The lawnmower survey (tools/scenarios_lawnmower.py: 10 waypoints at 10 m, 1 knot,
# 0.3 m/s cross current) over 20 sensor seeds and 3 path-following heading gains
# (WPNAV_HKP, default 200 N m/rad). docs/CAMPAIGNS.md has the table and the plots.
#   auv sweep params/campaigns/lawnmower-heading-gains.yaml --plot --csv --json
name: lawnmower-heading-gains
scenario: lawnmower
seeds: 0-19
plant: none
params:
  WPNAV_HKP: [100, 200, 300]
time_limit_s: 1800
