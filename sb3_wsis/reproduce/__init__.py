"""``wsis reproduce``: the seed's experiments as cached, parallel jobs, and their report."""
