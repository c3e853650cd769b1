"""The tables' error type, apart from the model so that reading it imports no JAX."""


class TableError(ValueError):
    """A fitted scene or parameter table that cannot be read; the message names the file."""
