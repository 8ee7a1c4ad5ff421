# curvature from synthetic logged speed and lateral acceleration (Eq 4.51), driven by the RWD touring car. Run: lsd-ocp lap tracks/logged_example.yaml
name: logged_example
description: curvature from synthetic logged speed and lateral acceleration (Eq 4.51)
vehicle: ../configs/rwd_touring_car.yaml
method: qss
source: sources/logged_example.yaml
friction: 1.0          # road friction scale lambda_mu (Sec 7.3.1)
