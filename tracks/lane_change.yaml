# lane change of thesis Sec 7.2.2, driven by the RWD touring car. Run: lsd-ocp lap tracks/lane_change.yaml
name: lane_change
description: lane change of thesis Sec 7.2.2
vehicle: ../configs/rwd_touring_car.yaml
method: qss
source: sources/lane_change.yaml
friction: 1.0          # road friction scale lambda_mu (Sec 7.3.1)
