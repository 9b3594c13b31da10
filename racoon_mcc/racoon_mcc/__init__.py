"""Mission Control Center: operator console, tele-operation, Rerun dashboard (thesis §2.2.1, §2.3.5).

The console, teleop and dashboard arrive with issue 8; metadata only for now."""
