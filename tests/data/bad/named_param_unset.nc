; error: 2:5: named parameter #<depth> is used before it is set
G1 Z#<depth> F100
