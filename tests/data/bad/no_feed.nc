; error: 2:1: G01 with no feed rate: program F
G1 X10
