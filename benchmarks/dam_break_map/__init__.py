"""Dam-break stability map rung: the issue grid of Courant, c0/U and re/l0."""
