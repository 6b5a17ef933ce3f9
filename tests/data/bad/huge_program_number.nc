; error: 2:1: program number 999999999999 is not a whole number from 0 to 99999999
O999999999999
G0 X1
