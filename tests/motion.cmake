# cart motion: zigzag coverage planner, path follower, run progress, coverage map.
