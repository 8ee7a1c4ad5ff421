# Norisring street circuit (Nuremberg) (TUMFTM centreline), closed, driven by the RWD touring car. Run: lsd-ocp lap tracks/norisring.yaml
name: norisring
description: Norisring street circuit (Nuremberg) (TUMFTM centreline), closed
vehicle: ../configs/rwd_touring_car.yaml
method: qss
source: sources/norisring.yaml
friction: 1.0          # road friction scale lambda_mu (Sec 7.3.1)
