; error: 6:1: o110 endwhile without its o110 while (the innermost open structure is o120 if at line 4)
G21 G90 F100
o110 while [#1 LT 3]
o120 if [#1 EQ 1]
  G1 X#1
o110 endwhile
o120 endif
