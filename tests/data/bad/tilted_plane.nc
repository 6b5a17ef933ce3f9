; error: 2:1: G68.2: tilted working plane G68.2/G68.3/G68.4 is not supported; program in the work frame
G68.2 X0 Y0 Z0 I0 J30 K0
