; error: 2:7: negative feed F-100
G1 X1 F-100
