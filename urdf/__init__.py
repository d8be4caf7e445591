"""The URDFs bundled with underact, installed as the package data
``underact.model.bundled`` (see :func:`underact.models.path`)."""
