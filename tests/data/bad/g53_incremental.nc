; error: 2:5: G53 in incremental mode G91
G91 G53 G0 X0
