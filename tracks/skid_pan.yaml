# 150 m radius skid pan of thesis Sec 6.3.2, driven by the RWD touring car. Run: lsd-ocp lap tracks/skid_pan.yaml
name: skid_pan
description: 150 m radius skid pan of thesis Sec 6.3.2
vehicle: ../configs/rwd_touring_car.yaml
method: qss
source: sources/skid_pan.yaml
friction: 1.0          # road friction scale lambda_mu (Sec 7.3.1)
