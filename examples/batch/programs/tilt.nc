(A five-axis pass: the head-table has no A axis)
G21 G90 G94 G17
G00 X0 Y0 Z5 A0 B0
G01 Z0 F600
G01 X20 Y5 A10 B5
G01 X40 Y0 A0 B0
G00 Z5
M30
