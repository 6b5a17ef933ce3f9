(A 3-axis ramp as CAM writes it: a long pass, then short blocks climbing out)
G21 G90 G94 G17
G00 X0 Y0 Z5
G01 Z0 F600
G01 X64.5
G01 X65.25 Z0.068
G01 X66 Z0.397
G01 X66.375 Z0.609
G00 Z5
M30
