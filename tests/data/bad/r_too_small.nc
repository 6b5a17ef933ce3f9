; error: 3:11: R5.0000 mm is less than half the chord 10.0000 mm
G0 X0 Y0
G2 X20 Y0 R5 F100
