from . import run

if __name__ == "__main__":  # (not where multiprocessing imports this module again)
    run()
