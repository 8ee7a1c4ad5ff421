# Default racing slick (lsd-ocp default): simplified 13-coefficient Magic Formula of thesis
# App. F (Eq F.1-F.14, Table F.1). The thesis does not give the slick's values; this set was
# calibrated (see docs/parameters.md) so that the QSS GG envelopes of the Table D.2 car follow
# the trends of thesis Table 5.2. At Fz0 = 3 kN: peak mu_x 1.64, mu_y 1.55, falling to 1.52 and
# 1.44 at 6 kN; peak slip ratio 0.117-0.143 (driving) growing with load and peak slip angle
# 7.3 -> 6.9 deg shrinking with load over 1-6 kN (App. F, Figs F.1-F.2); Kx/Fz 39.5 -> 29.2
# and Ky/Fz 34.6 -> 32.6 /rad from 1 to 6 kN.
# Sign convention: positive slip angle gives positive lateral force (pKy1 > 0).
model: simplified
Fz0: 3000.0     # N, reference load (about the 2.9 kN static corner load of the 1200 kg car)
pKx1: 35.0      # Kx/Fz at Fz0, per unit slip ratio
pKx3: -0.18     # Kx/Fz falls with load: exp(-0.18 dfz)
pKy1: 138.5     # maximum Ky/Fz0, 1/rad (reached at Fz = pKy2*Fz0 = 24 kN)
pKy2: 8.0       # Ky/Fz = 34.1 /rad at 3 kN, 32.6 /rad at 6 kN
pCx1: 1.49      # longitudinal shape factor
pCy1: 1.45      # lateral shape factor
pDx1: 1.64      # longitudinal peak friction at Fz0
pDy1: 1.55      # lateral peak friction at Fz0
pDx2: -0.12     # d(mu_x)/d(dfz): -0.04 per +1 kN
pDy2: -0.11     # d(mu_y)/d(dfz): -0.037 per +1 kN
pEx1: -0.24     # longitudinal curvature factor
pEy1: 0.0       # lateral curvature factor
lambda_mu_x: 1.0
lambda_mu_y: 1.0
