"""Benchmarks: measuring tools, apart from the product (they print figures; tests never time)."""
