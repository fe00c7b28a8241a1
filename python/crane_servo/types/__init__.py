"""Base types every room uses: the controller configuration, its rules and its hash."""
