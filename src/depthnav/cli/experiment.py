"""``depthnav experiment``: PLACEHOLDER - being written."""


def register(sub) -> None:  # noqa: ANN001
    pass
