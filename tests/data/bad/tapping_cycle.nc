; error: 2:1: G84: tapping cycles G74/G84 are not supported (spindle-synchronised feed); expand them in CAM
G84 X1 Y1 Z-5 R2 F100
