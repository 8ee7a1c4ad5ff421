# 90-degree bend of thesis Sec 7.2.1, driven by the RWD touring car. Run: lsd-ocp lap tracks/bend_90.yaml
name: bend_90
description: 90-degree bend of thesis Sec 7.2.1
vehicle: ../configs/rwd_touring_car.yaml
method: qss
source: sources/bend_90.yaml
friction: 1.0          # road friction scale lambda_mu (Sec 7.3.1)
