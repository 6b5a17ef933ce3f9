; error: 3:1: G02 end radius 25.0143 mm differs from start 24.9857 mm (tol 0.0283 mm)
G0 X0 Y0
G2 X50 Y0 I24.9857 F100
