"""Pydantic schemas of the API, split by direction: `requests` (in) and `responses` (out)."""
