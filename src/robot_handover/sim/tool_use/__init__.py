"""MuJoCo scenes, procedural candidate tools and the execution of the no-tool and tool
skills of paper 004 on the cell's UR5e + 2F-85."""
