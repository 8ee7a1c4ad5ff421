# Example of a track from logged speed and lateral acceleration (thesis Sec 4.2.1, Eq 4.51).
# logged_example.csv is SYNTHETIC (not a real log): the bend of bend_90.yaml driven at a
# point-mass speed profile, sampled at 40 Hz, with noise added (see the comment in the file).
type: logged
file: logged_example.csv
closed: false
width: 10            # m, constant (the log has no track edges)
ay_positive: right   # SAE sign of the logged lateral acceleration
filter:
  order: 4                  # Chebyshev type II order
  attenuation_db: 40.0      # stopband attenuation per pass (applied forwards and backwards)
  stopband_wavelength: 10.0 # m: features shorter than this are removed
step: 1.0
