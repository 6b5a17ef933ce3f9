; error: 3:11: word I has no value
G0 X0 Y0
G2 X10 Y0 I