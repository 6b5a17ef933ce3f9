; error: 2:8: division by zero (1 / 0)
G0 X[1 / 0]
