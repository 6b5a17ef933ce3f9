; error: 5:1: M98 P7: subprograms nested deeper than 16 (recursion?)
M98 P7
M30
O7
M98 P7
M99
