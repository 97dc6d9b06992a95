# a spec that someone forgot to write

# nothing here
