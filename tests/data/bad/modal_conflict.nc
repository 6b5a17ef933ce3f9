; error: 2:5: G17 and G18 are in the same modal group
G17 G18 G0 X1
