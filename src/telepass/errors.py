"""The one error type telepass raises for a user mistake."""

MAX_KEY = 80  # characters of a key in a message (a --set key can be any length)
MAX_PROBLEM = 400  # characters of the problem, whatever value it echoes (a 20,000-row list)


class ScenarioError(ValueError):
    """A scenario file, override or option is wrong.

    The message is one line: where (file, built-in or ``--set``), which key, what is wrong;
    the key and the problem are cut to MAX_KEY and MAX_PROBLEM characters. The CLI prints it
    to stderr and exits with code 2.
    """

    def __init__(self, source: str, key: str | None, problem: str):
        self.source = source
        self.key = key
        self.problem = problem
        where = _printable(source)
        if key:
            where += f": {shortened(_printable(key), MAX_KEY)}"
        super().__init__(f"{where}: {shortened(problem, MAX_PROBLEM)}")


def shortened(text: str, limit: int = 60) -> str:
    """`text`, cut to `limit` characters: a 1 MiB value stays out of the one-line message."""
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def _printable(text: str) -> str:
    """`text`, or its repr when it holds a newline or another unprintable character."""
    return text if text.isprintable() else repr(text)
