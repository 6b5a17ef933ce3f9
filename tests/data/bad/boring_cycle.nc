; error: 2:1: G87: boring cycles G76/G87/G88 are not supported; expand them in CAM
G87 X1 Y1 Z-5 R2 F100
