"""adavlg services: the server side of the v1 contract."""
