"""What the track and the wheels feed into the model: random irregularity spectra and their
samples, measured profiles, and local defects (rail dips, dipped joints, wheel flats, polygons).
Imports only mbs.util."""
