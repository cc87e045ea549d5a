"""PyBullet robot harness: calls adavlg only through its public API, like a real robot."""
