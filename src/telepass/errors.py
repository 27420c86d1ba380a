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
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {problem}")
