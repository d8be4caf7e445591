"""The planning layer: trajectory optimization of swing-ups (CasADi + IPOPT)
and saved plans."""
