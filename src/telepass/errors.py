"""The one error type telepass raises for a user mistake."""


class ScenarioError(ValueError):
    """A scenario file, override or option is wrong.

    The message is one line: where (file, built-in or ``--set``), which key, what is wrong.
    The CLI prints it to stderr and exits with code 2.
    """

    def __init__(self, source: str, key: str | None, problem: str):
        self.source = source
        self.key = key
        self.problem = problem
        where = f"{_printable(source)}: {_printable(key)}" if key else _printable(source)
        super().__init__(f"{where}: {problem}")


def _printable(text: str) -> str:
    """`text`, or its repr when it holds a newline or another unprintable character."""
    return text if text.isprintable() else repr(text)
