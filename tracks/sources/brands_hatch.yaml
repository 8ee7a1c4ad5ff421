# Brands Hatch GP circuit, driven clockwise: TUMFTM racetrack-database centreline
# (LGPL-3.0, see ../data/SOURCE.md). Closed loop, 3904.5 m.
type: csv
file: ../data/BrandsHatch.csv
closed: true
reverse: false
smoothing: 20.0   # m: centreline wiggles of 20 m wavelength are halved (docs/tracks.md)
step: 1.0         # m
