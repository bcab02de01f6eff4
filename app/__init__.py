"""EMMA station: the viser UI, the FastAPI server, the job runner and the CLI."""
