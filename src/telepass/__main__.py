from telepass.cli import main

main()
