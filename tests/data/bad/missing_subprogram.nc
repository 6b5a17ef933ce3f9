; error: 2:1: M98 P55: no program O55 / %55 in this file
M98 P55
M30
