"""MuJoCo: the replay's scene, the ball and turf, the controllers, the step loop, rendering."""
