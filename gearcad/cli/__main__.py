from gearcad.cli import console

console()
