"""One error type for bad input: it names the file and, where known, the line."""


class InputError(Exception):
    """Bad user input (file content, option). str() is 'FILE:LINE: message'."""

    def __init__(self, path, line, message):
        self.path = str(path) if path is not None else None
        self.line = line
        self.message = message
        where = self.path or "<input>"
        if line is not None:
            where += f":{line}"
        super().__init__(f"{where}: {message}")
