; error: 2:8: L100000 is not a valid cycle repeat count (a whole number from 0 to 10000)
G81 X1 L100000 Z-1 R1 F10
