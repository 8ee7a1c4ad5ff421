# Red Bull Ring (Spielberg) GP circuit (TUMFTM centreline), closed, driven by the RWD touring car. Run: lsd-ocp lap tracks/spielberg.yaml
name: spielberg
description: Red Bull Ring (Spielberg) GP circuit (TUMFTM centreline), closed
vehicle: ../configs/rwd_touring_car.yaml
method: qss
source: sources/spielberg.yaml
friction: 1.0          # road friction scale lambda_mu (Sec 7.3.1)
