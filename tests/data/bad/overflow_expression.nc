; error: 2:4: word X has the non-finite value inf
G0 X[10 ** 400]
