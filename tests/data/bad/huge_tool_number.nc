; error: 2:1: T1e+20 is not a valid tool number (a whole number from 0 to 99999)
T100000000000000000000 M6
