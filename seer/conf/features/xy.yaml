# The paper's "lateral and longitude coordinates": s and d on the road's reference line.
name: xy
columns: [s, d]
