"""`hid_drake.drake_log.drop_drake_message`: the records with the text go, the others stay,
and the filter is installed once however often it is asked for."""

import logging

from hid_drake.drake_log import drop_drake_message


def test_a_dropped_message_is_filtered_once_and_others_pass(caplog):
    logger = logging.getLogger("drake")
    before = len(logger.filters)
    text = "a harmless message of this test"
    drop_drake_message(text)
    drop_drake_message(text)
    assert len(logger.filters) == before + 1
    with caplog.at_level(logging.WARNING, logger="drake"):
        logger.warning(f"Drake says: {text}, twice")
        logger.warning("Drake says something else")
    assert [r.getMessage() for r in caplog.records] == ["Drake says something else"]
