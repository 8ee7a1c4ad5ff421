# Brands Hatch GP circuit (TUMFTM centreline), closed, driven by the RWD touring car. Run: lsd-ocp lap tracks/brands_hatch.yaml
name: brands_hatch
description: Brands Hatch GP circuit (TUMFTM centreline), closed
vehicle: ../configs/rwd_touring_car.yaml
method: qss
source: sources/brands_hatch.yaml
friction: 1.0          # road friction scale lambda_mu (Sec 7.3.1)
