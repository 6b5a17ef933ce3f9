; error: 2:2: unexpected 'T' after '%'; a '%' line holds only a program number and comments
%TEXT
