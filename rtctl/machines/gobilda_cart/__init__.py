"""The gobilda_cart machine."""
