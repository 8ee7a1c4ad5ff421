# Default racing slick (lsd-ocp default): simplified 13-coefficient Magic Formula of thesis
# App. F (Eq F.1-F.14, Table F.1). The thesis does not give the 235/610R17 slick's values;
# these are a representative set chosen to match the targets in docs/tyre.md ("Default
# racing slick"): at Fz0 = 3 kN peak mu_x 1.62 and mu_y 1.60, falling 0.13 and 0.14 per +1 kN;
# peak slip ratio 0.091-0.112 (driving) growing with load and peak slip angle 7.6-5.7 deg
# shrinking with load over 0.5-6 kN; slip stiffness per unit load falling with load in both
# directions (the three behaviours App. F keeps).
# Sign convention: positive slip angle gives positive lateral force (pKy1 > 0).
model: simplified
Fz0: 3000.0     # N, reference load (about the 2.9 kN static corner load of the 1200 kg car)
pKx1: 45.0      # Kx/Fz at Fz0, per unit slip ratio
pKx3: -0.35     # Kx/Fz falls with load: exp(-0.35 dfz)
pKy1: 72.0      # maximum Ky/Fz0, 1/rad (reached at Fz = pKy2*Fz0 = 12 kN)
pKy2: 4.0       # Ky/Fz = 33.9 /rad at 3 kN, 28.8 /rad at 6 kN
pCx1: 1.60      # longitudinal shape factor
pCy1: 1.45      # lateral shape factor
pDx1: 1.62      # longitudinal peak friction at Fz0
pDy1: 1.60      # lateral peak friction at Fz0
pDx2: -0.39     # d(mu_x)/d(dfz): -0.13 per +1 kN
pDy2: -0.42     # d(mu_y)/d(dfz): -0.14 per +1 kN
pEx1: 0.2       # longitudinal curvature factor
pEy1: -0.3      # lateral curvature factor
lambda_mu_x: 1.0
lambda_mu_y: 1.0
