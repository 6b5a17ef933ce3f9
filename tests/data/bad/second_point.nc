; error: 2:8: number has a second decimal point
G0 X1.2.3
