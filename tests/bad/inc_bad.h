sphere 1 0 0 0
box 1 2
