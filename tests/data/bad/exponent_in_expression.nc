; error: 2:7: exponent notation ('1e3') is not NC syntax; write the number out (1000)
G1 X[1e3] F100
