"""The one error a bag gives a user: :class:`BagError`, a single line naming the file."""


class BagError(Exception):
    """A bag cannot be used; the message is one line naming the file and what is wrong."""


def reason(exc):
    """The first line of ``exc``'s message without a final full stop (its type if empty)."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text.rstrip('.')
