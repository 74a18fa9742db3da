"""localization layer."""
