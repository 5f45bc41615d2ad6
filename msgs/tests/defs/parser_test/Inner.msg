float64 x 2.5
