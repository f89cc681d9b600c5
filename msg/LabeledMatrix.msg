# A dense matrix with row and column labels (row-major data).
string[] rows                # row labels (blob ids)
string[] cols                # column labels (shape names)
float64[] data               # len(rows) * len(cols) values, row-major
