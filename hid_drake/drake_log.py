"""Drake's log: filtering out a known, harmless message of Drake's ``"drake"`` logger."""

import logging

__all__ = ["drop_drake_message"]


class _DropDrakeMessage(logging.Filter):
    """Drops Drake log records that contain ``text``."""

    def __init__(self, text: str):
        super().__init__()
        self.text = text

    def filter(self, record) -> bool:
        return self.text not in record.getMessage()


def drop_drake_message(text: str) -> None:
    """Filter the records containing ``text`` out of the "drake" logger (installed once per
    text, however often it is called)."""
    logger = logging.getLogger("drake")
    if not any(isinstance(f, _DropDrakeMessage) and f.text == text for f in logger.filters):
        logger.addFilter(_DropDrakeMessage(text))
