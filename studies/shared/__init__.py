"""What the studies' scripts share (``studies/README.md``)."""
