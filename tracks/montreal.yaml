# Circuit Gilles Villeneuve (Montreal) (TUMFTM centreline), closed, driven by the RWD touring car. Run: lsd-ocp lap tracks/montreal.yaml
name: montreal
description: Circuit Gilles Villeneuve (Montreal) (TUMFTM centreline), closed
vehicle: ../configs/rwd_touring_car.yaml
method: qss
source: sources/montreal.yaml
friction: 1.0          # road friction scale lambda_mu (Sec 7.3.1)
