"""``python -m campaign``: same as ``clutter-campaign``."""

from campaign.app import main

main()
