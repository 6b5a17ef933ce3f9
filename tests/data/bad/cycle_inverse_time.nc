; error: 3:1: G81 cannot run under G93 inverse time
G93
G81 X1 Y1 Z-5 R2 F100
