; error: 2:1: M98 needs P, the program number
M98 L2
