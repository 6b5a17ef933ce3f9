; error: 3:1: G81 hole bottom Z2.0000 mm is above the R plane 1.0000 mm
G0 Z5
G81 X1 Y1 Z2 R1 F100
