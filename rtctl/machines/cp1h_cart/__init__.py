"""The cp1h_cart machine."""
