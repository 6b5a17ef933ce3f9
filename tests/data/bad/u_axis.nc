; error: 2:10: W axis words are not supported (ndcomp machines have X Y Z A B C)
G1 X1 F1 W2
