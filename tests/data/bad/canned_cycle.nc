; error: 3:1: G83: canned cycles (G73, G74, G81-G89) are not supported; expand them in CAM
G0 Z5
G83 X1 Y1 Z-10 R2 Q1 F100
