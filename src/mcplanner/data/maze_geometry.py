"""Maze geometry shared by data collection, planning and plots: cells, BFS distances, oracle subgoals.

The OGBench maze env runs a Python BFS on every `get_oracle_subgoal` call; here all-pairs BFS distances are
computed once per maze, so the oracle is a table lookup with the same answer (tests check it against the env).
"""

import collections

import numpy as np

_NEIGHBOURS = ((-1, 0), (0, -1), (1, 0), (0, 1))  # the env's order, which decides ties


class MazeGeometry:
    """Cell <-> xy maps and BFS tables of one OGBench maze (maze_map: 1 = wall, 0 = free)."""

    def __init__(self, maze_map, maze_unit=4.0, offset=(4.0, 4.0)):
        self.maze_map = np.asarray(maze_map, dtype=np.int64)
        self.unit = float(maze_unit)
        self.offset = np.asarray(offset, dtype=np.float64)
        rows, cols = self.maze_map.shape
        self.free_cells = [(i, j) for i in range(rows) for j in range(cols) if self.maze_map[i, j] == 0]
        self._index = {ij: k for k, ij in enumerate(self.free_cells)}
        self.dist = self._all_pairs_bfs()  # [n_free, n_free], -1 where unreachable
        self.next_cell = self._oracle_table()  # [n_free(start), n_free(goal)] -> index of the subgoal cell

    @classmethod
    def from_env(cls, env):
        u = env.unwrapped
        return cls(u.maze_map, u._maze_unit, (u._offset_x, u._offset_y))

    # Coordinates.
    def xy_to_ij(self, xy):
        """Cell indices of xy points [..., 2] -> ([...], [...]), as the env's truncating map."""
        xy = np.asarray(xy, dtype=np.float64)
        i = np.floor((xy[..., 1] + self.offset[1] + 0.5 * self.unit) / self.unit).astype(np.int64)
        j = np.floor((xy[..., 0] + self.offset[0] + 0.5 * self.unit) / self.unit).astype(np.int64)
        return i, j

    def ij_to_xy(self, ij):
        i, j = ij
        return np.array([j * self.unit - self.offset[0], i * self.unit - self.offset[1]], dtype=np.float64)

    def in_wall(self, xy):
        """True where a point [..., 2] lies in a wall cell or outside the map."""
        i, j = self.xy_to_ij(xy)
        rows, cols = self.maze_map.shape
        inside = (i >= 0) & (i < rows) & (j >= 0) & (j < cols)
        wall = np.ones(i.shape, dtype=bool)
        wall[inside] = self.maze_map[i[inside], j[inside]] == 1
        return wall

    def cell_index(self, ij):
        return self._index[tuple(int(v) for v in ij)]

    # Graph.
    def _all_pairs_bfs(self):
        n = len(self.free_cells)
        dist = -np.ones((n, n), dtype=np.int64)
        for src, ij in enumerate(self.free_cells):
            dist[src, src] = 0
            queue = collections.deque([ij])
            while queue:
                i, j = queue.popleft()
                for di, dj in _NEIGHBOURS:
                    nb = (i + di, j + dj)
                    k = self._index.get(nb)
                    if k is not None and dist[src, k] < 0:
                        dist[src, k] = dist[src, self._index[(i, j)]] + 1
                        queue.append(nb)
        return dist

    def _oracle_table(self):
        n = len(self.free_cells)
        table = np.zeros((n, n), dtype=np.int64)
        for s, (i, j) in enumerate(self.free_cells):
            for g in range(n):
                best = s
                for di, dj in _NEIGHBOURS:
                    k = self._index.get((i + di, j + dj))
                    # Unreachable cells have distance -1 in the env's map too and so win the comparison there;
                    # mirror that exactly.
                    if k is not None and self.dist[g, k] < self.dist[g, best]:
                        best = k
                table[s, g] = best
        return table

    def oracle_subgoal(self, start_xy, goal_xy):
        """The env's `get_oracle_subgoal(start_xy, goal_xy)[0]`, as a table lookup."""
        s = self._index[tuple(int(v) for v in self.xy_to_ij(start_xy))]
        g = self._index[tuple(int(v) for v in self.xy_to_ij(goal_xy))]
        return self.ij_to_xy(self.free_cells[self.next_cell[s, g]])

    def oracle_direction(self, xy, goal_xy):
        """The unit vector from xy toward its oracle subgoal: OGBench's PointMaze collection rule before noise."""
        direction = self.oracle_subgoal(xy, goal_xy) - xy
        return direction / (np.linalg.norm(direction) + 1e-6)

    def cells_at_distance(self, ij, steps):
        src = self.cell_index(ij)
        return [self.free_cells[k] for k in np.flatnonzero(self.dist[src] == steps)]

    def vertex_cells(self):
        """Free cells that are not straight hallway cells (OGBench's goal cells for navigate data)."""
        m = self.maze_map
        out = []
        for i, j in self.free_cells:
            vertical = m[i - 1, j] == 0 and m[i + 1, j] == 0 and m[i, j - 1] == 1 and m[i, j + 1] == 1
            horizontal = m[i, j - 1] == 0 and m[i, j + 1] == 0 and m[i - 1, j] == 1 and m[i + 1, j] == 1
            if not (vertical or horizontal):
                out.append((i, j))
        return out
