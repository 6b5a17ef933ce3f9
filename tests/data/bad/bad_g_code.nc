; error: 2:1: G01.5 is not a G code of this dialect
G1.5 X1
