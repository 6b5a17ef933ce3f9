; error: 2:4: unexpected '$' where a word was expected
G0 $X1
