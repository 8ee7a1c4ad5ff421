# Road-friction study of thesis Sec 7.3.1 with the transient OCP (Ch. 7): minimum time through
# the 90-degree bend (Sec 7.2.1) at 100 %, 85 % and 70 % grip, locked axle, coarse 4 m mesh.
# About 10-30 s a point on one core; the friction is an NLP parameter, so every point after a
# worker's first reuses that worker's IPOPT solver.
# Run: lsd-ocp sweep configs/sweeps/transient_example.yaml
name: transient_example
description: bend_90 minimum time against road friction lambda_mu, locked differential
parameters:
  track.friction: [1.0, 0.85, 0.7]     # lambda_mu, scales both tyre friction peaks
metric:
  type: transient
  track: ../../tracks/bend_90.yaml     # its vehicle (the RWD touring car) is the base
  settings:
    step: 4.0                          # m, mesh step (the default 0.5 m takes minutes)
    diff: locked                       # exact locked axle (plate LSD 'car' mode: see docs)
