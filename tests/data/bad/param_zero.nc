; error: 2:1: #0 is the null parameter and cannot be set
#0 = 5
