"""``python -m campaign.tune``: same as ``clutter-tune``."""

from campaign.tune.app import main

main()
