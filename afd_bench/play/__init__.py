"""A person plays a domain in the terminal, and every finished game becomes demonstrations.

``boards`` says how a domain is drawn and played (keys, idle action, default clock),
``recorder`` adds each finished game to a demonstrations file at once with its clock, and
``terminal`` runs the curses session (``afd-bench play``).
"""

from afd_bench.play.boards import Board, board_for
from afd_bench.play.recorder import Game, Recorder, game_seed
from afd_bench.play.terminal import play_session

__all__ = ["Board", "Game", "Recorder", "board_for", "game_seed", "play_session"]
