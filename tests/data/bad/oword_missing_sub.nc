; error: 3:1: o<missing> call: no o<missing> sub in this file and no missing.ngc in . (--subroutine-path adds folders)
G21 G90 F100
o<missing> call [1]
M2
