# Motorsport Arena Oschersleben: TUMFTM racetrack-database centreline
# (LGPL-3.0, see ../data/SOURCE.md), points in driving order. Closed loop, 3692.3 m.
type: csv
file: ../data/Oschersleben.csv
closed: true
reverse: false
smoothing: 20.0   # m: as Brands Hatch (docs/tracks.md)
step: 1.0         # m
