float64 position  # commanded gap between the fingers, m
float64 max_effort  # the most force the fingers may exert, N (<= 0: no limit)
