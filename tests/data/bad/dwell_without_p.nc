; error: 2:1: G04 needs the dwell time P [s]
G4
