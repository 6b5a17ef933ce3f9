; error: 3:1: G01 under G93 inverse time needs F in the block
G93 G1 X1 A10 F20
X2 A20
M30
