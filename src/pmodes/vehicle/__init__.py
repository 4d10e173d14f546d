"""Vehicle side of pMODES (temporary init, replaced below)."""
