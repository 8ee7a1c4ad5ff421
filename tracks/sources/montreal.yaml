# Circuit Gilles Villeneuve (Montreal): TUMFTM racetrack-database centreline
# (LGPL-3.0, see ../data/SOURCE.md), points in driving order. Closed loop, 4357.5 m.
type: csv
file: ../data/Montreal.csv
closed: true
reverse: false
smoothing: 20.0   # m: as Brands Hatch (docs/tracks.md)
step: 1.0         # m
