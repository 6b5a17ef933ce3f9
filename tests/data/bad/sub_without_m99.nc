; error: 5:0: subprogram 2 ends without M99
M98 P2
M30
O2
G0 X1
