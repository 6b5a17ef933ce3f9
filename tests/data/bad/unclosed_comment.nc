; error: 2:7: comment '(' not closed on its line
G0 X1 (no end
