; error: 2:10: word Y appears twice in the block (first at column 4)
G1 Y1 F1 Y2
