; error: 2:6: SQRT[-4] is outside the function's domain
G0 X SQRT[-4]
