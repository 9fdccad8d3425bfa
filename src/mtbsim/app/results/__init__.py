"""Results on disk: the self-describing result, reading a saved folder back, the
netCDF layout, exports (CSV, MAT, Parquet) and a population's files."""
