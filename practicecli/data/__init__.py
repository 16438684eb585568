"""Data files of the package (rates.json: the cost model's measured rates)."""
