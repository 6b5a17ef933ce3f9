; error: 2:1: macro control flow (IF) is not supported
IF [#1 EQ 0] GOTO 5
