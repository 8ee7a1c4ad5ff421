# Replay of a QSS lap's speed profile (thesis Sec 5.3) by the closed-loop driver on the
# 90-degree bend of Sec 7.2.1: the target speed is the QSS speed at the distance travelled.
# Run: lsd-ocp sim tracks/manoeuvres/qss_replay.yaml
name: qss_replay_bend_90
description: closed-loop replay of the QSS speed profile on the 90-degree bend
vehicle: ../../configs/rwd_touring_car.yaml
path: ../sources/bend_90.yaml
speed:
  kind: qss_lap
  map_points: 25
start_speed: 30.0         # m/s at the start of the open track
sim:
  step: 0.01
  linearise_every: 0.1
