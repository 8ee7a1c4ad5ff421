# Motorsport Arena Oschersleben (TUMFTM centreline), closed, driven by the RWD touring car. Run: lsd-ocp lap tracks/oschersleben.yaml
name: oschersleben
description: Motorsport Arena Oschersleben (TUMFTM centreline), closed
vehicle: ../configs/rwd_touring_car.yaml
method: qss
source: sources/oschersleben.yaml
friction: 1.0          # road friction scale lambda_mu (Sec 7.3.1)
