; error: 2:4: word X has no value
G0 X Y1
