; error: 2:7: I word with no G02/G03 to use it
G1 X1 I2 F100
