"""PLACEHOLDER benchmark module - being written."""


def add_arguments(parser) -> None:  # noqa: ANN001
    pass


def run(args) -> int:  # noqa: ANN001
    raise SystemExit("not yet written")
