"""The recorder: the bolt's topics to an MCAP file (:mod:`.mcap`), its command (:mod:`.cli`)."""
