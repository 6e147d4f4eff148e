"""Control (paper Sec. VI and VII-B): costs (eqs. 5-8), the one-step MPC, baseline controllers, the
command guard, the success rule and the closed-loop evaluation. Plain numpy; no rclpy here."""
