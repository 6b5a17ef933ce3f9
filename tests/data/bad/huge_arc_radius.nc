; error: 3:8: R9.39074e+62 mm is larger than any machine's arc (at most 1e+06 mm); program a line
G21 G90 G17 G0 X0 Y0
G2 X30 R[EXP[145]] F100
