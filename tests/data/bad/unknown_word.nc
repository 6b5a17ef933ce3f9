; error: 2:1: unknown word 'GOTOX'; words are one letter and a value
GOTOX 10
